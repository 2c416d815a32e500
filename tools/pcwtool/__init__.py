"""pcwtool: bench tools for the pcw robot over any python-can interface."""
