// The example shop's own code (not part of the embed): it logs every advisor event with its
// detail and puts the size of an add-to-cart into the product's cart line.
const kEvents = ["ready", "recommend", "select", "add-to-cart", "close", "error"];
const log = document.getElementById("log");
window.__advisorEvents = [];

for (const advisor of document.querySelectorAll("bodyfit-size-advisor")) {
  for (const type of kEvents) {
    advisor.addEventListener(type, (event) => {
      window.__advisorEvents.push({ advisor: advisor.id, type, detail: event.detail });
      const item = document.createElement("li");
      item.textContent = `${advisor.id} ${type} ${JSON.stringify(event.detail)}`;
      log.append(item);
      if (type === "add-to-cart")
        document.querySelector(`[data-cart="${advisor.id}"]`).value = `size ${event.detail.size}`;
    });
  }
}
