"""The runtime's pure maths (numpy; qpsolvers for the setpoint QP).

SISO transition maps, convex polygons, setpoints in closed form, target ticks, event
windows.
"""
