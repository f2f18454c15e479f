import sys

from schemalang.cli import main

if __name__ == "__main__":
    sys.exit(main())
