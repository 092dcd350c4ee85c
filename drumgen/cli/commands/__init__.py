"""The verbs of ``drumgen``, one module each; each function takes the parsed arguments and
returns the exit code (:mod:`drumgen.cli.exits`)."""
