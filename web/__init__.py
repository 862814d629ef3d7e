"""The browser dashboard: static HTML/CSS/ES modules served by the app at ``/``."""
