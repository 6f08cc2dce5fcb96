"""LTI mathematics of the controllers (no Drake diagram here): each law's transfer function is written
once in this package and realised as Drake primitives in ``tensdrake.systems.controllers``.

Signal convention (the whole package): a controller's inputs are the plant's measured outputs, its
outputs the plant's actuator inputs, named like the plant's signals (``y_<cable>`` tensions in N,
``u_<cable>`` piezo strokes in m, positive lengthening the transducer, which lowers the tension), and
it is connected with *positive* feedback: u = C(s) y. Every law's sign is chosen for that connection.
"""
