"""Speed-against-error measurements; ``kirispoon report`` assembles them."""
