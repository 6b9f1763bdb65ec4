"""`epuck-mas`: the whole system from one command (sim, lab, flash, report)."""
