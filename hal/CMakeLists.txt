# hal/: see README.md
