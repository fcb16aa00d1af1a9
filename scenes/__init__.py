"""Newton scene building: the Aliengo model, gate frames and ground, for N worlds."""
