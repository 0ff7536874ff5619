"""What the browser sees: the static pages and the viser review scene.

:mod:`frontend.web` is the router the backend includes after ``/api``: the pages (designs and
jobs, upload, job progress, plan) from ``frontend/static`` and the 3D review at ``/viser``,
whose websocket it proxies to the viser server of :mod:`frontend.review`. The review's
sessions read the service over its REST API, like the pages do; the frontend imports the
planner, never the backend.
"""
