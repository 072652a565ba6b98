"""What users start: the ``snake-taichi`` command line and the live window."""
