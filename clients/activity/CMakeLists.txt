# CLI commands for activity
