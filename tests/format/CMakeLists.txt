# tests for format
