"""``nnbs bench``: the benchmark rows, each measured in a subprocess, and their report."""
