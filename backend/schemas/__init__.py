"""API schemas, one family per resource (``XCreate``, ``XPublic``, ``XsPublic``)."""
