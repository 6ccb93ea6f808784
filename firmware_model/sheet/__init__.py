"""The sheet's mechanics: the paper's force model (:mod:`.kirigami`) and its catenary
closed forms and fits (:mod:`.catenary`)."""
