"""The PICO 4 Ultra / XRoboToolkit capture format: its file layout and contract (``format``), parsing (``parse``),
checks (``checks``), conversion to the wbdata world (``convert``) and the reader (``reader``)."""
