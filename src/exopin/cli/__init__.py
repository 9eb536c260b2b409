"""The command line: ``exopin <verb>`` and what every script shares (one ``error:`` line)."""
