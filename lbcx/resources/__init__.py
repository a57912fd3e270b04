"""The machine's resources a run uses: the threads of torch's and the BLAS/OpenMP pools, sized to the
cores the job was given (:mod:`~lbcx.resources.threads`), and peak memory (:mod:`~lbcx.resources.memory`)."""
