"""The finite element solver: a server process that answers the coupling master's commands."""
