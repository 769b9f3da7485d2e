"""Plant models with the flipflap C core in the loop: trials, paper reproduction, sweeps."""
