"""What connects the world and the solver: data collection, scoring, (later) the agent loop."""
