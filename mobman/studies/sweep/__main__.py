"""``python -m mobman.studies.sweep CONFIG --out DIR ...``: the same command as ``mobman sweep``."""

from mobman.studies.sweep.cli import main

if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
