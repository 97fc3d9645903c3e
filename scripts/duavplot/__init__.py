"""duav's plotting and reporting tools: the paper's figures from run logs (figures.py, cli.py),
the F-SMFC laws in numpy for surfaces (laws.py), and the reproduction study (study.py)."""
