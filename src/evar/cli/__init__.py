"""The ``evar`` command: parse, call the layers, print. No logic of its own."""
