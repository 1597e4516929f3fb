"""Scenarios shipped inside the package.

``planar_arm`` (the default of ``taskqp demo``) and ``joint_limits`` use the
planar chain built in code, so they run from any installation, in any folder.
The pieces that scenario files share are in :mod:`taskqp.scenario.helpers`.
"""
