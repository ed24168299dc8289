# core/eval: see the headers in this directory.
