"""The compiled kernel: state arrays, parameters, one step, run until done. Nothing else."""
