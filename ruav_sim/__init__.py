"""The bench orchestrator: ``ruav-sim`` (a scenario flown by separate processes), its figures and summaries."""
