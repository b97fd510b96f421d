"""`python -m celwater ...` (and the `celwater` script pip installs): the package's own command."""
import os
import pathlib
import sys


def command() -> pathlib.Path:
    """The celwater binary of this package."""
    return pathlib.Path(__file__).resolve().parent / "bin" / "celwater"


def main() -> None:
    binary = str(command())
    os.execv(binary, [binary, *sys.argv[1:]])


if __name__ == "__main__":
    main()
