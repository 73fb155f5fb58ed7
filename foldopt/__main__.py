"""``python -m foldopt``: the same as the ``foldopt`` command."""

from foldopt.cli import main

if __name__ == "__main__":
    main()
