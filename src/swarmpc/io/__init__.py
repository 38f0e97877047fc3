"""Run folders: writing them atomically, reading them back, and the metrics of summary.json."""
