"""``teleweld extrapolate``: placeholder until the extrapolation core lands."""
