"""Running simulations off the event loop: the executor interface, its backends, the run manager."""
