"""Training and evaluation of learned controllers for the rotor_gym environments (SB3)."""
