"""The integrators of one engagement: the reference (scipy Radau, the oracle) and the fast
compiled solver, with the stick-slip switching both share."""
