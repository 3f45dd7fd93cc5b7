"""What a user looks at: tables, figures, the video (raster and MuJoCo renderers), the HTML index."""
