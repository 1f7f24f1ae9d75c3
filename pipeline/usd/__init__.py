"""USD stage -> scene IR: the loader (loader.py) and one module per kind of prim it reads."""
