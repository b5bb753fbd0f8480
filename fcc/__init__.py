"""The flight control computer: estimation, control, guidance, steering behaviours, missions (issue 4 onward)."""
