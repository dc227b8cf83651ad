"""Studies built on simulations: the paper's scenarios, the dynamic-interaction and robustness studies, and sweeps."""
