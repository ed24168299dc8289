# core/topology: see the headers in this directory.
