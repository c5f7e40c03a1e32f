"""`python -m swarm_common.dialect`: generate and install the dialect, print where."""

from swarm_common.dialect import install

print(f"acoapf dialect: {install()}")
