"""Ground-truth worlds (what the rover drives, not what the orbital map shows) and onboard sensing."""
