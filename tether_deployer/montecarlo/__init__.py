"""Monte Carlo dispersion analysis of the delivery: `tether-deployer montecarlo`.

  dispersions  the dispersions file (YAML): a distribution per MissionConfig key, checked whole
               before any work; the per-sample draw (a seed per sample, not per worker)
  chunk        one task: the samples of a chunk through the mission (batch integrator, or
               simulate's full model per sample) and the entry to the ground (core.descent)
  engine       the driver: Dask (a LocalCluster, or a scheduler's address), Parquet per chunk
               (typed columns, nulls, the run in the schema metadata), the run's state; the
               caps (workers, tasks, scheduler schemes)
  worker_setup preloaded into LocalCluster workers: they leave SIGINT to the driver
  cli          the command: --overwrite, the completeness marker, SIGINT/SIGTERM
  summary      percentiles, the 99 % footprint ellipse, failure fractions, rank correlations
  figures      histograms, the footprint on latitude/longitude, the sensitivities
"""
