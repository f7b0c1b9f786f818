"""Numbers published in Hur & Roth (CVPR 2020), as data: ``published.csv`` and its typed loader."""
