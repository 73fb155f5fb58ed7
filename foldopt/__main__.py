"""``python -m foldopt``: the same as the ``foldopt`` command."""

from foldopt.launch import main

if __name__ == "__main__":
    main()
