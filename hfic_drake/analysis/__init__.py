"""Pure functions of results: the metrics, the speed study, the figures and the reports."""
