"""The `blockc` command: parses the command line, calls the API, prints results and errors.
"""
