"""``python -m validation.cli``: the ``nnbs`` command."""
import sys

from .main import main

sys.exit(main())
