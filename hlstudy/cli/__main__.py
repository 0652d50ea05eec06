"""``python -m hlstudy.cli``: the console script."""

from hlstudy.cli.main import main

if __name__ == "__main__":
    raise SystemExit(main())
