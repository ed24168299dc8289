# core/data: see the headers in this directory.
