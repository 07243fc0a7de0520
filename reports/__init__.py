"""HTML reports (issue 5): not built yet. Reports will read plain records, never the store or an engine."""
