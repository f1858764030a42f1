"""``python -m sparsescan``: the command line, as the ``sparsescan`` script runs it."""

from .cli import main

main(prog_name="sparsescan")
