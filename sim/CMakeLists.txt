# sim/: see README.md
