"""The ``predik`` command line: a thin layer over the library."""
