"""The studio's routes, one module per resource; each exports ``routes``.

- :mod:`.reference`: labels, characters (descriptor, geoms, forward kinematics), scenes
- :mod:`.presets`: the bundled presets (list, read, copy into ``specs/``)
- :mod:`.specs`: the workspace's specs and ``POST /api/check``
- :mod:`.poses`: saved and built-in poses
- :mod:`.runs`: training runs and their metrics (HTTP and WebSocket)
- :mod:`.play`: a run's model to draw and the live play WebSocket

Handlers read the shared :class:`anima.studio.state.Studio` through
:func:`anima.studio.state.studio_of`; :mod:`.errors` turns exceptions into the JSON
error answers, :mod:`.bodies` reads request bodies.
"""
