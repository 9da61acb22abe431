"""What the runtime reads and writes.

The artifact (vetted before any data is read), the layout shared with the writer, atomic
files, run logs.
"""
