# lcmtypes/: see README.md
