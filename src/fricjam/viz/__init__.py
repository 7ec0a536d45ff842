"""Pictures: the plots of the paper, the study figures and report, drawings of packings and
modes.  matplotlib is imported lazily by each drawing function."""
