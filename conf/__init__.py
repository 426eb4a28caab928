"""Hydra configs of bipedrl (top-level conf/, packaged as bipedrl.conf in the wheel)."""
