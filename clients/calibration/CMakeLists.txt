# CLI commands for calibration
