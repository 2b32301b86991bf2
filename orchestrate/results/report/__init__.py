"""report.html, one self-contained page per run: ``html`` renders it, ``folder`` gathers its
content from a result folder, ``graph_svg`` draws the system graph."""
