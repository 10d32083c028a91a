"""cosim: the `pupu3` command line, result files, plots, and (later) the fmpy master."""
