"""Model-mismatch discovery: compare an upset recording with the planar model, locate, name and fit
the missing physics (see docs/diagnosis.md)."""
