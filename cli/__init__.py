"""bakery's command-line front end (click): parsing, progress, exit codes; the work is in bakery/."""
