"""HTML reports: plain records in, one self-contained page out (reports.render.render)."""
