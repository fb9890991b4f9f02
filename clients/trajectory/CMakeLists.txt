# CLI commands for trajectory
