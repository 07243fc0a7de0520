"""Running and keeping results: evolution runs, the SQLite store, records for reports."""
