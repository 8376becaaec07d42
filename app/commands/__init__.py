"""One module per ``remp-app`` subcommand: its parser (``add_parser``) and its function.
:mod:`app.cli` only registers them."""
