"""pcwsim: numpy reference model, plant model, and the SIL/HIL simulators of the pcw robot."""
