"""Reports: the paper reproduction (runs, targets table, Markdown/HTML document)."""
