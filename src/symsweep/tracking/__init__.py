"""Where results go: MLflow runs, the one table writer (Markdown, CSV, rich), the collated row of
a cell that tables, scans and compare read, and the plots.
"""
