"""Batch simulator for parametric studies: one process steps the HIL stub's world models, the
state server's map engine and the agent host's controller (through its Python bindings) in
lockstep, deterministic for a seed. No firmware, ptys or bus: the same models and the same
controller code as the full stack, hundreds of times faster."""
