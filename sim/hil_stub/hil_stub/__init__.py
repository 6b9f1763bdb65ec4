"""HIL stub: a simulated arena whose virtual e-pucks run the real firmware core behind
pseudo-terminals, with a motion-capture stream (see sim/hil_stub/README.md)."""
