"""The applications on the twin: the command line, its tables, the report, the paper's
claims and the benchmark."""
