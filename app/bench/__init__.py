"""Benchmarks: jobs and rows, ``results.csv``, the summary and plots, the local and Ray
executors, and the paper's protocol of ``remp-app reproduce`` with its report (the
subcommands themselves: :mod:`app.commands.bench`, :mod:`app.commands.reproduce`)."""
