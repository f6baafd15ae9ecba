"""Problem scripts: the paper's figures as importable modules (``run``, ``plot``, ``main``)."""
