"""Tools of the EPD-DEM LAMMPS plugin: plugin registration, runs and post-processing."""
