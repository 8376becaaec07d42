"""remp-app: the command line, configuration, benchmarks and reports."""
