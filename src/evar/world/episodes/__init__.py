"""Episodes: records and their gzip JSON files, sampling and difficulty scoring, split
statistics, and the pre-sampled training-episode pool."""
