# SPDX-License-Identifier: GPL-3.0-or-later
"""What the user sees: the settings on the object and the preferences (props), Add / Remove / Rebind with undo and
reports (operators), and the panel in Properties > Object (panel)."""
