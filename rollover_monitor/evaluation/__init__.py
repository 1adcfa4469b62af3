"""Warning quality: labelled recordings scored through the monitor core and the baseline alarms."""
