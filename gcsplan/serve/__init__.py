"""``gcsplan serve``: plan on a map in the browser, re-planning as the mission is edited (docs/serve.md).

Modules (imported explicitly, so the command line loads the web framework only for ``serve``):

* :mod:`~gcsplan.serve.command` - the command's options and body;
* :mod:`~gcsplan.serve.server` - the Starlette application: the page, the JSON API, latest-edit-wins planning;
* :mod:`~gcsplan.serve.documents` - the page's mission document (the YAML schema) and the files dropped on it;
* :mod:`~gcsplan.serve.tiles` - an MBTiles file as map tiles.

The page itself is ``static/`` (with Leaflet vendored in ``static/vendor/leaflet``: no CDN at run time).
"""
