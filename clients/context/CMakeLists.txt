# CLI commands for context
