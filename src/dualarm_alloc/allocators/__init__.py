"""The allocators, in the order the data flows through them.

``closed_form``
    Eq. (10) and the exact torque.
``options``
    :class:`~dualarm_alloc.allocators.options.QPOptions`, the QP's options, validated once.
``problem``
    Building the backend-free prioritised problem of one allocation.
``hierarchy``
    The strict and weighted drivers that solve it level by level, and ``boxls``.
``backends``
    The QP solvers behind the drivers, one module each, in a registry.
``default_path``
    The specialised exact path of the default problem, with one entry point.
``qp``
    :func:`~dualarm_alloc.allocators.qp.allocate_qp`, which ties them together.
"""
