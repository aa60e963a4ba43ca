"""``python -m fahv``: the ``fahv`` command line."""

from fahv.cli import main

if __name__ == "__main__":  # pragma: no cover
    main()
