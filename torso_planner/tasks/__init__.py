"""Tasks built from phases: lift from the floor, pick and place, the grasp, the payload capability map, export of files and figures."""
