"""simvehicle"""
