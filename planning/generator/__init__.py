"""The case generator: random rearrangement cases that are feasible by construction.

- :mod:`planning.generator.random_cases` - the entry points (``generate_case``, ``generate_cases``)
  and the witness builder of normal cases;
- :mod:`planning.generator.hard` - the witness schedule of hard cases (dependency cycles
  closed by buffer moves);
- :mod:`planning.generator.scene` - the working scene and its free-space tests;
- :mod:`planning.generator.shapes`, :mod:`planning.generator.models` - random footprints and
  solid models;
- :mod:`planning.generator.density` - fitting a hard case's objects to its table;
- :mod:`planning.generator.workspaces` - the named tables and the per-case draw of ``mixed``.
"""
