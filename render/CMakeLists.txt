# Renderer: EGL context, drawing, readback, encoding, plots. (being written)
