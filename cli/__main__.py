"""`python -m cli`: the `bakery` command."""

from cli.entry import main

main()
