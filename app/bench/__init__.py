"""Benchmarks: jobs and rows, the local and Ray executors, and ``remp-app reproduce``
(the paper's protocol) with its report."""
