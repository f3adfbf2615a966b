"""Flight controllers behind one interface (cascade PID, PD-ADRC)."""
