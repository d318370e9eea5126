"""The lowest layer: errors, numbers as text, records, files, caches, colour seam; no rendering."""
