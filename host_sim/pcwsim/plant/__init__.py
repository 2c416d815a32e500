"""Plant model: the robot's rigid bodies with slipping wheel-ground contacts, and its drives."""
