"""The reproduction study behind docs/reproduction.md (scripts/reproduce.sh): runs duav_run over
the paper's scenarios and sweeps (study.py) and writes the report and its figures (report.py)
with the duav package's plots."""
