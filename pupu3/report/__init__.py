"""Pictures and pages: PNG figures of forces and co-simulations, the sizing and sweep reports."""
