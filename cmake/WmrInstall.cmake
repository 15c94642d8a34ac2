# cmake --install layout and Debian packages: see below (filled in next).
