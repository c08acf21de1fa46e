"""``python -m robot_agent SCENARIO --robot ID``: run one robot's onboard computer."""

import sys

from robot_agent.main import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
