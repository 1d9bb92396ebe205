"""``python -m nnbs.cli``: the ``nnbs`` command."""
import sys

from .main import main

sys.exit(main())
