"""``python -m deploy``: the launch harness."""

import sys

from deploy import prefork

if __name__ == "__main__":
    from deploy.cli import main  # with every child's modules

    if sys.argv[1:2] == ["run"] and prefork.enabled():
        prefork.fork_here()  # before any Zenoh session: the run's children are forks of this process
    try:
        code = main(sys.argv[1:])
    finally:
        prefork.close_all()  # when this command ends, no process of it is left
    sys.exit(code)
