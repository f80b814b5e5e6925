"""A small in-memory cache of what is derived from objects, kept by their identity.

The closed loop derives things from the objects it is given (the kernel's model
matrices, the observer's size checks, a whole prepared loop) that depend on those
objects only. They are kept per process in an :class:`IdentityCache`: keyed by the
objects' ``id`` (and by the settings, by value), each entry holds the objects
themselves, so that their ids are not reused while it lives, and a hit is returned only
when the cached objects *are* the ones given (an ``id`` alone may belong to a new object
after the old one was freed). The caches are bounded: a process uses a few
configurations, the oldest entry goes first.
"""

__all__ = ["IdentityCache"]


class IdentityCache:
    """Bounded cache of values derived from objects, keyed by their identity.

    Examples
    --------
    >>> cache = IdentityCache(size=2)
    >>> a, b = [1.0], [1.0]
    >>> cache.put((id(a), "x"), (a,), "from a")
    >>> cache.get((id(a), "x"), a), cache.get((id(a), "x"), b)
    ('from a', None)
    >>> cache.put((id(b), "x"), (b,), "from b"); cache.put(("c",), (), "c")
    >>> len(cache), cache.get((id(a), "x"), a)      # the oldest went first
    (2, None)
    """

    def __init__(self, size=16):
        self._entries = {}
        self._size = size

    def get(self, key, *objects):
        """The value kept under ``key`` when its objects are ``objects`` (by identity),
        else None."""
        entry = self._entries.get(key)
        if entry is None or len(entry[0]) != len(objects):
            return None
        for kept, given in zip(entry[0], objects):
            if kept is not given:
                return None
        return entry[1]

    def put(self, key, objects, value):
        """Keep ``value`` under ``key`` with the ``objects`` it was derived from."""
        if key not in self._entries and len(self._entries) >= self._size:
            del self._entries[next(iter(self._entries))]
        self._entries[key] = (tuple(objects), value)

    def clear(self):
        """Forget every entry."""
        self._entries.clear()

    def __len__(self):
        return len(self._entries)
