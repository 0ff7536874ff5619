"""What the browser sees: the static pages and the viser review scene."""
