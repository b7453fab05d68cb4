"""``hexaplan bench``: speed figures with ratios to baselines measured in the same run."""
