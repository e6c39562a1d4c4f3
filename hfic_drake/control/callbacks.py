"""Output-port callbacks that do not keep their system alive.

pydrake 1.51.1 holds the `calc` callback of `DeclareVectorOutputPort` and
`DeclareAbstractOutputPort` in C++ (a std::function), out of the garbage collector's sight
(fixed in Drake 1.56, #24852): given a bound method, the system refers to itself through
C++ and is never freed, nor anything it refers to. `weak(self._calc)` is the same callback
holding its system weakly (the C++ system lives as long as its Python object, so the
callback never outlives it); a tick pays one Python call more (about 0.1 us).
"""

import weakref


def weak(method):
    """The bound `method` as a function of the same arguments that holds its object
    weakly."""
    function, owner = method.__func__, weakref.ref(method.__self__)

    def call(*args):
        return function(owner(), *args)

    return call
