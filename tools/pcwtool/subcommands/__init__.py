"""One module per subcommand, each with `add_subparser(subparsers)` (the cantools layout).

cli.py finds the modules here by name; adding a subcommand is adding a file.
"""
