"""Numbers from records: ISE and the other metrics, the linearised closed loop's poles."""
