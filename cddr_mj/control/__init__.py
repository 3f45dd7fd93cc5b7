"""What commands the cables: the controllers (PI, SMC, Fuzzy-SMC), the fuzzy surface and its figures, the references."""
