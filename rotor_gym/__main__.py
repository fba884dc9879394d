"""``python -m rotor_gym`` runs the ``rotor-gym`` command line."""

from rotor_gym.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
