"""The bottom floor: errors, atomic file writes, progress counters, signal handling, JSON
conversion and the package version. Imports nothing else of drumgen."""
