"""``python -m workcell_server``: run the workcell computer."""

import sys

from workcell_server.main import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
