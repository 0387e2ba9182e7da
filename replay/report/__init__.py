"""Reports and statistics: tables, intervals, rankings, plots."""
