"""tensdrake: tensegrity manipulators with active vibration suppression, on Drake.

This package holds the model data and the mathematics (statics, kinematics, FEM); it does not build
Drake diagrams (see the ``systems`` and ``diagrams`` packages).
"""

from .model import Cable, Joint, ModelError, Node, Piezo, Platform, Strut, Tensegrity  # noqa: F401

__version__ = "0.1.0"
