"""CLI subcommands: each module has HELP, configure(parser), run(args) -> int."""
