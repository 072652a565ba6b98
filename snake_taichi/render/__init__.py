"""Pictures: frames through Taichi GGUI's offscreen window, PNG, video and plots.

``vulkan`` probes for a driver; ``painter`` draws the particles and bodies; ``video``
writes frames and ``swim.mp4``; ``png`` encodes frames; ``text`` stamps labels;
``plots`` draws the thrust and diagnostics figures.
"""
