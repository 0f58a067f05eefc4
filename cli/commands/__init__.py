"""The commands of `bakery`, one module each (cli/main.py registers them)."""
