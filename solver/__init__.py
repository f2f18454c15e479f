"""Learning schemas (OR-Tools) and planning over the grounded schema network (SAT)."""
