// Swagger UI on the server's own OpenAPI description (no network beyond it).
window.ui = SwaggerUIBundle({url: '/openapi.json', dom_id: '#swagger-ui', deepLinking: true});
