"""Pure physics: the typed vehicle parameters, friction laws, driveline, damper, actuation
chain, engine, tyre and brake, thermal network, linear analysis."""
