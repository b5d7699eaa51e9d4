"""Dense correspondence descriptor (paper Sec. III-A-2, Dense Object Nets) trained in simulation."""
