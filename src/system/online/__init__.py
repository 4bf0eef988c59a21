"""The online vision-assisted BCI of chapter 4 (4.2, 4.5): an EEG stream, the decoders on
moving windows, object detection, the state machines of Algorithms 2 and 3, and grasp
execution on the simulated IRB 120, with a simulated user, event logs and Tables 4.6-4.8."""
