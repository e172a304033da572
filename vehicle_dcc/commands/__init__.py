"""Subcommands of the vehicle-dcc CLI, one module each (see vehicle_dcc.cli)."""
