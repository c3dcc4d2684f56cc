"""`python -m faultlab --out docs/reliability.md [--only NAME ...]`: run the fault campaign."""

from .campaign import main

if __name__ == "__main__":
    raise SystemExit(main())
