"""The command line (`ctrsim`, ctrsim.cli.main): a thin shell over the Python API."""
