"""The only places that create GL contexts: EGL and OSMesa headless contexts (and the GLFW window).
"""
