"""Preloaded into each LocalCluster worker (engine.Cluster): the worker ignores SIGINT.

A Ctrl-C at a terminal goes to the whole process group: the driver ends the run (its summary
marked incomplete) and closes the cluster, which stops the workers; a worker of its own would
only print a KeyboardInterrupt traceback from inside distributed.
"""

import signal
import threading


def dask_setup(worker) -> None:  # distributed's preload hook
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
