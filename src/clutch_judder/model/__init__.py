"""Pure physics: friction laws, driveline, damper, actuation chain, engine, linear analysis."""
