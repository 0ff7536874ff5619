"""Running jobs: the child process that plans, its supervisor, and the executors around it."""
