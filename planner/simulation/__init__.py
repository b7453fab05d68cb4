"""Physics check in MuJoCo (``pip install 'hexaplan[sim]'``), off the planning path."""
