"""URDF in and out: robot files from URDFs (``pip install 'hexaplan[urdf]'``) and back.

``urdf_source`` reads the file (the one module on the parser), ``leg_chains`` finds the
six legs, ``leg_fit`` fits each to hexaplan's coxa-femur-tibia leg and proves the fit by
FK, ``urdf_import`` writes the robot file and ``urdf_writer`` the URDF of a robot.
"""
