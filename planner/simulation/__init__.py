"""Physics check in MuJoCo (optional: ``pip install 'hexaplan[sim]'``); off the planning path.
"""
