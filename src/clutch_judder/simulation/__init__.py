"""One engagement simulated: the take-up from rest to lock-up with the chosen solver."""
