"""The physiologist's protocols, computed on the exact steady states (``steady_state``, harmonic balance)."""
