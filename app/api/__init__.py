"""The REST API under /api/v1: routes translate HTTP to service calls and back."""
