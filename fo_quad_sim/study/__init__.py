"""Studies: the paper's grids and tables, delay margins, round-off ensembles, the report."""
