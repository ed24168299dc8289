# core/render: see the headers in this directory.
