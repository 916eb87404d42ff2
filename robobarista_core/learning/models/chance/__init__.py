"""``chance``: a random training trajectory (the paper's first row)."""
