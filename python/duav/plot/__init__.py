"""duav's plots: the paper's figures from runs (figures.py), any columns of any runs against time
(columns.py), the F-SMFC laws in numpy for surfaces (laws.py), and the command duav-plot
(cli.py)."""
