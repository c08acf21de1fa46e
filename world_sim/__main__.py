"""``python -m world_sim SCENARIO``: run the simulated world."""

import sys

from world_sim.main import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
