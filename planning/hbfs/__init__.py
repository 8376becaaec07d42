"""HBFS, the paper's hierarchical best-first search: ours (:mod:`planning.hbfs.search`, with
refinements and parallel restarts) and Alg. 1 as published (:mod:`planning.hbfs.paper`)."""
